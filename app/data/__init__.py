"""Tabulated reference data carried into the project, each table with its source."""
