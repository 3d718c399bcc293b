"""Predictive terrain-following controller node."""
