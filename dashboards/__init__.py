"""dashboards: Rerun blueprints and reports drawn from recordings."""
