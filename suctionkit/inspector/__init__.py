"""The viser browser inspector: see why a suction grasp was chosen or rejected.

``drawing`` holds pure functions (arrays in, segments, colours and text out); ``app`` holds the
:class:`Inspector`, a thin front over a ``viser.ViserServer``. viser is imported only when an
inspector starts.
"""
