"""Documents made from runs: the thesis' experiments (:mod:`.experiments`), their
reproduction report (:mod:`.reproduce`), the plotly figures (:mod:`.plots`,
:mod:`.planning_plots`) and the guided lessons (:mod:`.lessons`) with their handout
(:mod:`.handout`, its texts through :mod:`.markdown`). Stands on the engine and the batch
runner."""
