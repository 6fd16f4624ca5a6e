"""pedipush.planning package."""
