"""A controller's settings, read-only (MppiController.settings, LmpcController.settings, ...).

A controller allocates and plans with the settings it was built with, so assigning to them after
the build could not take effect (a new `samples` or `horizon` would not resize its buffers): the
view reads every attribute of the settings and refuses every assignment, naming what to do instead.
copy.copy(view) (or view.copy()) is an ordinary, editable settings object to build a new one with.
"""
import copy as _copy


class SettingsView:
    __slots__ = ("_settings", "_owner")

    def __init__(self, settings, owner):
        object.__setattr__(self, "_settings", settings)
        object.__setattr__(self, "_owner", owner)

    def __getattr__(self, name):
        return getattr(object.__getattribute__(self, "_settings"), name)

    def __setattr__(self, name, value):
        owner = object.__getattribute__(self, "_owner")
        raise AttributeError(
            "%s.settings.%s: read-only, the controller plans with the settings it was built with; "
            "edit a copy (s = c.settings.copy(); s.%s = ...) and build a new controller with it"
            % (owner, name, name))

    __delattr__ = __setattr__

    def copy(self):
        """An editable copy of the settings (their own class)."""
        return _copy.copy(object.__getattribute__(self, "_settings"))

    def __copy__(self):
        return self.copy()

    def __deepcopy__(self, memo):
        return self.copy()

    def __reduce__(self):
        return (_copy.copy, (self.copy(),))

    def __eq__(self, other):
        if isinstance(other, SettingsView):
            other = object.__getattribute__(other, "_settings")
        return object.__getattribute__(self, "_settings") == other

    __hash__ = None

    def __repr__(self):
        return repr(object.__getattribute__(self, "_settings"))

    def __dir__(self):
        return sorted(set(dir(object.__getattribute__(self, "_settings"))) | {"copy"})


_VIEW_TYPES = {}


def _view_type(cls):
    # One view type per settings class, with its class's _fields and _table, so code that walks
    # type(settings)._fields reads a view like the settings themselves.
    if cls not in _VIEW_TYPES:
        attrs = {"__slots__": (), "__doc__": "%s, read-only (r2r._settings_view)" % cls.__name__}
        for name in ("_fields", "_table"):
            if hasattr(cls, name):
                attrs[name] = getattr(cls, name)
        _VIEW_TYPES[cls] = type(cls.__name__ + "View", (SettingsView,), attrs)
    return _VIEW_TYPES[cls]


def read_only_settings(controller_cls):
    """Replaces controller_cls.settings (the C++ controller's own settings, by reference) by a
    property that returns a read-only view of a copy."""
    getter = controller_cls.settings.fget

    def settings(self):
        s = _copy.copy(getter(self))
        return _view_type(type(s))(s, controller_cls.__name__)

    settings.__doc__ = ("the settings the controller was built with, read-only (assigning raises); "
                        "settings.copy() is an editable copy to build a new controller with")
    controller_cls.settings = property(settings)
