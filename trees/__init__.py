"""Behaviour trees of the IPD: nodes (one class per action or condition) and tree builders."""
