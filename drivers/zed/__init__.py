"""drivers.zed package."""
