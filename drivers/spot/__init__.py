"""drivers.spot package."""
