"""Golden runs: the guard of the archive's cache key (spec hash + mesocrete.__version__).

A small specimen at a fixed seed is run with each solution method and its curve and
summary are compared, to a tight tolerance, with the numbers stored in <case>.json for the
version that produced them. Regenerate with `python -m tests.golden.regenerate`.
"""
