"""pedipush.perception package."""
