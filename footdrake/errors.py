"""One error type for bad input, so the command line can report it in one line."""


class InputError(Exception):
    """Bad user input: a malformed file or a bad option.

    The command line prints ``footdrake: error: <source>: <field>: <message>`` and exits
    with status 2.
    """

    def __init__(self, source: str, field: str, message: str):
        super().__init__(f"{source}: {field}: {message}")
        self.source = str(source)
        self.field = str(field)
        self.message = str(message)
