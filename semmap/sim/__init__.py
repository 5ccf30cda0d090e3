"""Office-building simulator (provisional)."""
