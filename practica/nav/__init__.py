"""Reactive navigation with potential fields: the maths, two reference controllers, scenarios.

- :mod:`practica.nav.fields`: pure, vectorised forces and laser geometry (the notebook tests these);
- :mod:`practica.nav.naive`: the textbook controller; :mod:`practica.nav.improved`: the fixes;
- :mod:`practica.nav.scenario`: the scenario YAML format; the suite is ``practica/scenarios``;
- :mod:`practica.nav.runner`: run a controller on a scenario and measure it;
  :mod:`practica.nav.metrics`: the measures; :mod:`practica.nav.cli`: ``practica nav``.

Controllers follow docs/controller_contract.md, so a student's file runs in the same runner.
"""
