"""What a user starts: the command line (:mod:`.cli`, :mod:`.plan_cli`), the browser
workbench (:mod:`.server`, :mod:`.gui`) and the benchmarks (:mod:`.bench`). The top floor."""
