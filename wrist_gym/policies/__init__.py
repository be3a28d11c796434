"""Policies trained with stable-baselines3 on the wrist-gym environments (zip + JSON metadata)."""
