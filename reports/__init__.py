"""reports: the CLI and reproducible campaign reports (nothing imports reports)."""
