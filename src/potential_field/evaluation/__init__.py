"""Metrics, leave-one-out evaluation, paper-style reports and the training-seed spread."""
