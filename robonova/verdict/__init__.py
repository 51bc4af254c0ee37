"""What a gait table is worth, and the one verdict every consumer shares (docs/architecture.md)."""
