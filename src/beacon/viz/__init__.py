"""Pictures: BEV maps and views with points projected (used by the data, evaluation and prediction tools)."""
