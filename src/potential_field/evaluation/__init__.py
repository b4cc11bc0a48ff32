"""Metrics, leave-one-out evaluation and paper-style reports."""
