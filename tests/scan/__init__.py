"""Tests of amrdock.scan."""
