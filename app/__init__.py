"""app — Romeo and the application: model, robot backends, control thread, demos, UI, CLI."""
