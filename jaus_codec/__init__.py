"""A standalone JAUS RA 3.3 codec and UDP framing. Imports nothing of ipd."""
