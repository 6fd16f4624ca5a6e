"""pedipush.control package."""
