"""Potential labels and dense potential fields."""

from potential_field.fields.potential import potential_values, potential_values_batch

__all__ = ["potential_values", "potential_values_batch"]
