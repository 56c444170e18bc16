"""Flight logs: the columns every flight records (simulated or live) and the writer."""
