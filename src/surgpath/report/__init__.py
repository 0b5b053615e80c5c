"""surgpath.report."""
