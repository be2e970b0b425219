"""The browser app: a viser view over ``teleop_core.Teleoperator`` (no control law lives here).

``teleop-demo`` (or ``python -m app``) serves it; ``app.cli.build`` makes it without
starting it, for tests.
"""
