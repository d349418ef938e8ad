"""Work on a class's gradebook after the grading: what ``practica grades ...`` does.

The grading (:mod:`practica.grading`) runs students' code and writes the gradebook CSV, its
reports and its sidecar of maxima. Everything here reads those files only, never runs student
code, so it is quick and safe to repeat: rescoring with a new rubric, merging hand-scored items,
exporting for an LMS.
"""
