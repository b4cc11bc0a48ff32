"""Thin DVC stage entry points: parse the stage selectors, read params.yaml, call the library.

Importing the package first pins the numerical libraries' instruction set (potential_field.isa), before
any stage imports numpy, torch, numba or cv2."""

import potential_field.isa  # noqa: F401  (first: sets environment variables the libraries read on import)
