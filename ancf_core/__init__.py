"""The ancf-beam solver core: scenes, model building, IDAS integration, results, plots, CLI."""

__version__ = "0.1.0"
