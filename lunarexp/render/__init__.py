"""Offscreen rendering and videos of stored traversals.

``renderer`` picks the GL backend and draws frames, ``replay`` simulates a stored
traversal again (checked against its stored samples), ``video`` overlays and encodes.
Import ``lunarexp.render.renderer.select_gl_backend`` first thing in a program that renders:
MuJoCo and PyOpenGL fix their GL platform when first imported.
"""
