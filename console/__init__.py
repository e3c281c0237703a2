"""omnisurf console package."""
