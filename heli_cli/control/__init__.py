"""The adaptive RBF controller of the paper, its barrier terms and variants."""
