"""The FMU log of the process: FMI callbacks whose logger keeps each instance's warnings and errors.

fmpy's native logger proxy formats messages and hands them to one Python callback per process:
the last one registered. So there is one log, created once and never freed (a freed callback
would leave the proxy calling into freed memory). Messages of instances that nobody here owns
are printed, as fmpy's default logger does.
"""

import ast
import ctypes
import functools
import re

from fmpy import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Warning,
    printLogMessage,
)
from fmpy.logging import addLoggerProxy


class FmuLog:
    def __init__(self):
        self._messages = {}  # instance name -> messages of warning level and worse

        def log(env, instance, status, category, message):
            name = instance.decode("utf-8", "replace") if instance else ""
            if name not in self._messages:
                printLogMessage(env, instance, status, category, message)
            elif status >= fmi2Warning:
                self._messages[name].append(message.decode("utf-8", "replace"))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))

    def own(self, name):
        """Keep the messages of instance `name` (from now on, and no earlier ones)."""
        self._messages[name] = []

    def release(self, name):
        self._messages.pop(name, None)

    def last(self, name):
        """The last warning or error of instance `name`, on one line."""
        messages = self._messages.get(name)
        return _one_line(messages[-1]) if messages else None


# pythonfmu reports a Python exception as "<Fatal >py exception encountered: [method] PyObject_CallMethod"
# followed by the exception's repr on the next line, e.g. ValueError('memory_in is empty').
_PYTHONFMU_EXCEPTION = re.compile(r"(?:Fatal )?py exception encountered: \[\w+\] \w+\s*\n\s*\w+\((.*)\)\s*", re.S)


def _one_line(message):
    """The message itself, without pythonfmu's wrapping; other messages with their lines joined."""
    match = _PYTHONFMU_EXCEPTION.fullmatch(message)
    if match:
        try:
            argument = ast.literal_eval(match.group(1))
        except (ValueError, SyntaxError):
            argument = None
        if isinstance(argument, str):
            return " ".join(argument.split("\n"))
    return "; ".join(line.strip() for line in message.splitlines() if line.strip())


@functools.cache
def fmu_log():
    return FmuLog()
