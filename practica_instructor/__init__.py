"""The instructor's edition of practica: the answers, where only instructors and graders install them.

- :mod:`practica_instructor.fields`: the reference graded pieces of Assignment 3 (laser to world
  points, attractive and repulsive forces with their potentials, force to twist);
- :mod:`practica_instructor.naive`: the textbook controller built on them (the answer to A3 as a
  controller);
- :mod:`practica_instructor.improved`: the library's improvement machinery
  (:mod:`practica.nav.improved`) on the reference pieces (the answer to the optional part).

The repository is the instructor's edition: the same ``pyproject.toml`` installs this package
beside ``practica``. ``practica release OUT`` builds the tree students clone without it (and
without ``instructor/``), and refuses to write a release in which any function named like a
graded piece does more than raise ``NotImplementedError``.
"""
