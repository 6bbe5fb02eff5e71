"""The paper, read: its printed equations and tables, compared with the derivation.

The erratum of ``pendgen verify`` is rendered from the comparison.
"""
