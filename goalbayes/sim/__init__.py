"""goalbayes.sim."""
