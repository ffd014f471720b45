"""Built-in skills and backend adapters: they use the executive's protocols, hardware and perception."""
