"""The ``chargehand`` command line: the one place that wires missions, skills and backends."""
