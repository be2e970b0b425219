"""The browser app: a viser view over ``teleop_core`` (no control law lives here).

It arrives with the closed loop; until then this package holds nothing.
"""
