"""omnisurf benchmarks: they print their figures and never pass or fail on timing."""
