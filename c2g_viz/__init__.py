"""c2g-viz: the viser web viewer over c2g_core."""
