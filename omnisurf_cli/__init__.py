"""The omnisurf command line."""
