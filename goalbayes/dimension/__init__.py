"""goalbayes.dimension."""
