"""The quadruped: model, kinematics, terrains, leg motions and the k-library (§III-A, §IV)."""
