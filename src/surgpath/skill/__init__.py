"""surgpath.skill."""
