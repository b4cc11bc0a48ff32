"""Predictors: the kinematic baselines, the potential-field rollout and its samplers, and predictions for
tracks of your own (``predict``, also as an MLflow model)."""
