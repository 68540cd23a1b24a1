"""Learners shared by the levels: DQN, NEAT, SB3 wrappers and baselines."""
