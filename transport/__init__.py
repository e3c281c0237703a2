"""omnisurf transport package."""
