"""goalbayes.irl."""
