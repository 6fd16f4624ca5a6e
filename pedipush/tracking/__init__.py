"""pedipush.tracking package."""
