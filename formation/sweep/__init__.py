"""`formation sweep`: many seeds and parameter values of one scenario, on a process pool or Ray.

Modules: `spec` (the sweep-file schema and its trials), `trial` (one trial in a worker: the
function both backends run), `local` (spawn process pool), `ray_backend` (the only module
importing ray), `stats` (t-based confidence intervals), `aggregate` (results.csv and the
summary table), `plot` (summary.png, matplotlib), `runner` (ties them together), `cli`
(`add_parser`). Nothing is imported here, so `formation --help` stays fast.
"""
