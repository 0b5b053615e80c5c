"""surgpath.metrics."""
