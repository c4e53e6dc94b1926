"""The process's exceptions, apart from the machine that raises and catches them and the steps that raise them."""


class Interrupted(Exception):
    """The worker's generation is over (pause, abort, fault, teleop): stop quietly, the step stays current."""


class StepFailed(Exception):
    """A step cannot go on: the process faults with this reason."""
