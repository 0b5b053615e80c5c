"""surgpath.tracking."""
