"""experiments: typed experiment configs, plug-in registry, runner, metrics, reports and CLI."""
