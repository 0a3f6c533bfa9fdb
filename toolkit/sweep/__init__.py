"""Sweeps: many closed-loop episodes and replays at once, on a local process pool or a Ray cluster.

A spec (``spec.py``) names a grid of episodes; each episode has a key (``keys.py``) from its world or
dataset content, its config and the model versions; ``episode.py`` runs one the way the CLI does;
``runner.py`` schedules them on an executor (``executors.py``) and writes one Parquet row per finished
episode (``rows.py``), so a killed sweep resumes where it stopped; ``report.py`` turns the rows into
one HTML page. See docs/scale.md.
"""
