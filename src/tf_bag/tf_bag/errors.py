"""The one error class of :mod:`tf_bag`."""


class BagError(ValueError):
    """A bag could not be written, read or interpreted.

    The message names what failed and where (file, offset, topic or field), so that a
    user can find the damage without a debugger.
    """


class BagDamageWarning(UserWarning):
    """Damage a reader recovered from (the readable messages were used); the CLI prints it as one line."""
