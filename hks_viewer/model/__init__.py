"""Session state of the window (meshes, spectra, picks, t-range, view): plain Python, no widgets."""
