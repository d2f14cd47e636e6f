"""The OpenCascade adapter: the only package of gafd-cad that imports OCP.

Everything outside ``gafd_cad.occ`` sees OpenCascade shapes as opaque handles and
exchanges numpy arrays with these functions.  Every builder is checked
(``IsDone`` / ``HasErrors`` / ``IFSelect_RetDone``); a failure raises
:class:`gafd_cad.errors.OccError` naming the operation.
"""

from OCP.Standard import Standard_Failure

from ..errors import OccError

#: what an OpenCascade operation can raise: the adapter's own checks, and OCCT's exceptions
#: (``Standard_Failure`` and its subclasses, e.g. "Courbes non jointives" from a wire builder)
OCC_ERRORS = (OccError, Standard_Failure)
