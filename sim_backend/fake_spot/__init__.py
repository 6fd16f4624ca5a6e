"""sim_backend.fake_spot package."""
