"""Behavioural checks students run from the notebooks: one module per assignment."""
