"""Shared by every test folder: this folder is on sys.path (pytest's rootdir conftest), so
the test files import their command-line harness from ``cli_harness``."""
