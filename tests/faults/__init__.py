"""The fault catalogue as tests (see conftest.py)."""
