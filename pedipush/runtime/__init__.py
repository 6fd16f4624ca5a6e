"""pedipush.runtime package."""
