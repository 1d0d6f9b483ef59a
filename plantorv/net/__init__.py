"""Shared network clients (JSON over HTTP with retries) used by perception and knowledge backends."""
