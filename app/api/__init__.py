"""One blueprint per resource; views only parse, call ``latte`` and serialise."""
