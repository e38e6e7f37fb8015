"""Cage generators: bones + selection -> a cage polygon, and posed bones -> posed cage."""
