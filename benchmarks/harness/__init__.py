"""The benchmark harness behind ``benchmarks/exp*.py``: one module per concern.

- ``config``: the command-line dataclasses (presets, budgets, hyperparameters) and parsing.
- ``spec``: the plain data a run is made of (arms, experiment, final-evaluation hook).
- ``envs``: environments of a run and the episode recorder that counts its steps.
- ``trainers``: SB3 SAC/TD3 and morl-baselines CAPQL, as shipped, trained in chunks.
- ``pareto``: evaluation on the vector objectives with morl-baselines' utilities.
- ``logger``: CSV, TensorBoard and W&B logs, without duplicates across resumes.
- ``run``: one arm x seed, with checkpoints and stop requests.
- ``grid``: arms x seeds on local worker processes or Ray, progress bars, Ctrl-C.
- ``report``: plots, metrics.json and the summary table from the logs.
- ``cli``: the entry point the scripts share.
"""
