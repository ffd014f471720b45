"""The executive: missions, statechart compiler, runner, observers, CLI."""
