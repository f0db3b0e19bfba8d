"""Scenario harnesses above the suite: open-loop manoeuvres, stability cells, accuracy checks.

They build scenes (`debris_suite.suite.scene`) and step them with the physics layer's step
path; nothing below imports them.
"""
