"""Predictors: the baselines now, the potential-field rollout later."""
