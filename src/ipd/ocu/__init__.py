"""The operator side: the JAUS client every OCU tool uses and the terminal console."""
