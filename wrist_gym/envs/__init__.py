"""Gymnasium environments of wrist-gym (registered when ``wrist_gym`` is imported)."""
