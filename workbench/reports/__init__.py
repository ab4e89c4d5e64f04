"""Documents made from runs: the thesis' experiments (:mod:`.experiments`), their
reproduction report (:mod:`.reproduce`) and the plotly figures (:mod:`.plots`,
:mod:`.planning_plots`). Stands on the engine and the batch runner."""
