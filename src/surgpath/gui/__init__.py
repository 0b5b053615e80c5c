"""surgpath.gui."""
