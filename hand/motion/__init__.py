"""Natural motion: glove recordings, trajectories and the learned configuration space.

Glove loading and cleaning, joint-angle trajectories, the PCA configuration space with its
basis configurations and linear manifolds, synthetic natural motion and the shipped fixtures.
"""
