"""Warpers: part pixels + rest/posed mesh -> posed pixels."""
