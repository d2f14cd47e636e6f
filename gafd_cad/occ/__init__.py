"""The OpenCascade adapter: the only package of gafd-cad that imports OCP.

Everything outside ``gafd_cad.occ`` sees OpenCascade shapes as opaque handles and
exchanges numpy arrays with these functions.  Every builder is checked
(``IsDone`` / ``HasErrors`` / ``IFSelect_RetDone``); a failure raises
:class:`gafd_cad.errors.OccError` naming the operation.
"""
