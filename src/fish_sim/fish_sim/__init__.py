"""fish_sim package."""
