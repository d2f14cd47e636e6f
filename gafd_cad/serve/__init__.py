"""``gafd-cad serve``: the design flow as a web page on this machine (see :mod:`.app`); its jobs
run as batch parts (:mod:`.jobs`), their records in SQLite (:mod:`.store`)."""
