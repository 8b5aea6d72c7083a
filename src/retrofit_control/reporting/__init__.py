"""Figures and Markdown reports: the only package that imports matplotlib.
"""
