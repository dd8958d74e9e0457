"""Tiny imported structures for the bad-input tests: a two-mode modal model with
one hole (H1) and two measurement points (A, B)."""

#: A modal case; FREQS and EXC are filled in by the test.
MODAL_CASE = """[structure]
kind = "modal"
frequencies = FREQS
shapes = "shapes.csv"

[measurement]
points = ["A", "B"]

[excitation]
point = "EXC"

[[holes]]
location = "H1"
diameter = 0.01
depth = 0.012
"""
#: Its shapes.csv, a row a line.
SHAPES = ["location,mode_1,mode_2", "H1,0.1,0.2", "A,0.3,-0.1", "B,0.5,0.4"]
