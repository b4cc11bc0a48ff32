"""Thin DVC stage entry points: parse the stage selectors, read params.yaml, call the library."""
