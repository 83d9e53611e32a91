"""The one exception type users see: bad input, said in one line."""


class SpringOptError(ValueError):
    """Invalid input (problem file, task, design or option); the message is one line for the user."""
