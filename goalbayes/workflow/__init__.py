"""goalbayes.workflow."""
