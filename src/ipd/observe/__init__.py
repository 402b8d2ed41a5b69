"""Looking at runs: replay, dot, plots and the live status page."""
