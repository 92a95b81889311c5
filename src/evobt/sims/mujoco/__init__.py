"""The pick-and-place task in MuJoCo: a physics scene, a mobile manipulator, its
controllers, a particle filter, the tree's leaves and fault injection.

MuJoCo is imported lazily (see :func:`evobt.sims.mujoco.lib.load_mujoco`), so importing
evobt never needs it.
"""
