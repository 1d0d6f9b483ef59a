"""Benchmarks: ``make bench`` runs every ``bench/bench_*.py`` module and prints one table.

Each module defines ``run(quick: bool) -> list[Row]``. A row names what was measured, the time of
plantorv and of a named peer run side by side in the same process, and their ratio.
"""
