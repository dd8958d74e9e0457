"""Finite-element beam host co-simulating with the damper FMU (see issue 3)."""
