"""Stubs generated from proto/lidarcast/v1/lidarcast.proto."""
