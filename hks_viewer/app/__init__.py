"""Qt widgets and the PyVista scene (the only layer that imports Qt or VTK)."""
