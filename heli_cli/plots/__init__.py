"""Static figures in the layout of the paper's Figures 2-4 (matplotlib)."""
