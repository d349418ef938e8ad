"""A course built on practica: the assignments as data, the student release, own work.

The repository is the instructor's edition. :mod:`.registry` declares each assignment once (its
student files, the instructor sources they are generated from, what the release carries); the
grader, the batch gradebook, the release and the feedback files read it from there.
"""
