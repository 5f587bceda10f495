"""Figures for jaxpend's results (matplotlib, Agg backend)."""
