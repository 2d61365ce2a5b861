"""Application floor: the command line, the demo, case and sweep files, sweeps, design.

It may import every floor below it (the engine :mod:`rodmag`, :mod:`lattices`,
:mod:`validation`); the engine never imports it, so ``import rodmag`` stays light. Modules:
:mod:`~rodmag.app.cli` (``rodmag`` console command), :mod:`~rodmag.app.demo`,
:mod:`~rodmag.app.cases` (TOML case files), :mod:`~rodmag.app.schema` (one schema for every
input table), :mod:`~rodmag.app.sweep` (the sweep engine: names no evaluator),
:mod:`~rodmag.app.designs` (the lattice design evaluator), :mod:`~rodmag.app.inverse`,
:mod:`~rodmag.app.resources` (memory estimates checked before allocating).
"""
