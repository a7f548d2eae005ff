"""The malformed corpus is read by test_malformed.py; its .fz files are no property files."""

collect_ignore_glob = ["malformed/*.fz"]
