"""smc: a generic, vectorised sequential Monte Carlo (particle filter) framework."""

from smc.interfaces import Initial, Likelihood, Proposal, Resampler, TransitionPrior

__all__ = ["Initial", "Likelihood", "Proposal", "Resampler", "TransitionPrior"]
