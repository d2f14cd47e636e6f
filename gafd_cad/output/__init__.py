"""Output stage: the files a user gets (:mod:`.export`: STEP, STL, params.yaml, clash report),
report.json and its tables (:mod:`.report`), report.html (:mod:`.htmlreport`, pictures by
:mod:`.render`), all-or-nothing output folders (:mod:`.outdir`), and the rebuild of fingers from
an edited params.yaml (:mod:`.rebuild`)."""
