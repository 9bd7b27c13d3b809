"""Evaluation: the paper's experiments as tables and figures (tables), the attention-map figure
(explain), the regression suite (regress), the speed benchmark (bench) and the demo (demo)."""
