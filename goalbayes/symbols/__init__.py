"""goalbayes.symbols."""
