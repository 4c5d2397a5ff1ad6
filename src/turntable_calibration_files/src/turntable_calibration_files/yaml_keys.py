"""The one YAML key-path validator of the Python packages (the C++ twin: turntable_calibration_core's
yaml_keys.h). Every error names the file and the key path:

    ck = Checker("config/rig_nominal.yaml", ConfigError)
    c = ck.mapping(data["cameras"]["cam0"], "cameras.cam0", required=("image_width",), optional=("trigger",))
    ck.integer(c["image_width"], "cameras.cam0.image_width")
    -> ConfigError("config/rig_nominal.yaml: cameras.cam0.image_width: expected an integer, got 'wide'")
"""
import math


class Checker:
    """Typed reads of an already parsed YAML document; `error` is the exception class raised."""

    def __init__(self, source, error=ValueError):
        self.source = source
        self.error = error

    def fail(self, path, what):
        raise self.error("%s: %s: %s" % (self.source, path, what))

    # The two messages of mapping() (a package with its own wording overrides them).
    def missing(self, path):
        self.fail(path, "missing key")

    def unknown(self, path, known):
        self.fail(path, "unknown key (known here: %s)" % ", ".join(known))

    def mapping(self, value, path, required, optional=()):
        """A mapping with exactly the required keys and some of the optional ones."""
        if not isinstance(value, dict):
            self.fail(path, "expected a mapping, got %s" % type(value).__name__)
        unknown = sorted(set(value) - set(required) - set(optional), key=str)
        if unknown:
            self.unknown(path + "." + str(unknown[0]) if path else str(unknown[0]), list(required) + list(optional))
        for key in required:
            if key not in value:
                self.missing(path + "." + key if path else key)
        return value

    def number(self, value, path, positive=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, "expected a number, got %r" % (value,))
        v = float(value)
        if not math.isfinite(v):
            self.fail(path, "must be finite, got %r" % (value,))
        if positive and v <= 0:
            self.fail(path, "must be > 0, got %r" % (value,))
        return v

    def integer(self, value, path, minimum=1):
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, "expected an integer, got %r" % (value,))
        if minimum is not None and value < minimum:
            self.fail(path, "must be >= %d, got %r" % (minimum, value))
        return value

    def vector(self, value, path, n, kind="number"):
        if not isinstance(value, (list, tuple)) or len(value) != n:
            self.fail(path, "expected a list of %d %ss, got %r" % (n, kind, value))
        if kind == "integer":
            return [self.integer(v, "%s[%d]" % (path, i)) for i, v in enumerate(value)]
        return [self.number(v, "%s[%d]" % (path, i)) for i, v in enumerate(value)]

    def boolean(self, value, path):
        if not isinstance(value, bool):
            self.fail(path, "expected true or false, got %r" % (value,))
        return value

    def string(self, value, path):
        if not isinstance(value, str):
            self.fail(path, "expected a string, got %r" % (value,))
        return value
