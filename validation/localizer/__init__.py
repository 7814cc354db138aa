"""Laser localizer (robot software): triangulation methods and the dynamic localizer."""
