"""Controllers for the wrist-gym environments (imported as ``wrist_gym.controllers``)."""
