"""The course's deployments, each built from scratch as a course would: the student's Binder
environment from its ``binder/`` files, and the class JupyterHub of ``deploy/jupyterhub/``.

A stage of ``make test`` of its own (``make test-deploy``), after the main suite: these tests
install environments and start servers (minutes of pip and of a hub's spawns), which says nothing
about the library the main suite tests, and the main suite stays a few minutes long.
"""
