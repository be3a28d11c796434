"""Benchmarks of wrist-gym (imported as ``wrist_gym.benchmarks``)."""
