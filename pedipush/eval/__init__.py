"""pedipush.eval package."""
