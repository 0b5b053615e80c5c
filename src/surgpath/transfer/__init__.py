"""surgpath.transfer."""
