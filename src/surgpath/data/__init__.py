"""surgpath.data."""
