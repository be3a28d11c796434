"""Development studies of wrist-gym: timings, tuning and figures behind the docs' numbers.

Not part of the installed package (the wheel leaves this folder out); run from the repository root, e.g.
``python -m studies.controller_timing --help``. They use the installed runner library,
``wrist_gym.benchmarks``.
"""
