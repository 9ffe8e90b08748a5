"""Shipped teacher policies (filled by a later issue)."""
