"""The shipped policies: ``<name>.pt`` (the actor's tensors) + ``<name>.json`` (its card), in the safe format of
:mod:`wrist_gym.rl.policy_file`, found by what their cards say they were trained for (:mod:`wrist_gym.rl.shipped`)."""
