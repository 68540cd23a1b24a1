"""NEAT on the grid task (thesis 3.4, 4.2): neat-python config, batched evaluator, training, JSON genomes."""
