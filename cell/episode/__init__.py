"""One episode from capture to scan: its configuration tree, the run, the metrics, the report and its plots."""
