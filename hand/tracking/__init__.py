"""The hand's tracker plug-ins for :mod:`smc`: state space, priors, proposals, likelihoods."""
