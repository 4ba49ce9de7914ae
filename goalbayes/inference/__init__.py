"""goalbayes.inference."""
