# The code adrc-cosim's build appends to each FMU's slave script (cosim/fmubuild/fmu_guard.py
# reads this file after these two lines: GUARD_SOURCE). It runs inside the FMU, never in cosim.


# --- appended by adrc-cosim's build (cosim/fmu_guard.py): no exception may reach the C++ layer
import functools as _functools
import keyword as _keyword

from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

_GUARDED = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode",
            "terminate", "get_real", "get_integer", "get_boolean", "get_string", "set_real",
            "set_integer", "set_boolean", "set_string", "_get_fmu_state", "_set_fmu_state")
_INF = float("inf")
_NAN_OF = {"get_real": float("nan"), "get_integer": 0, "get_boolean": False, "get_string": ""}


def _cosim_fail(self, where, exc):
    if self.__dict__.get("_cosim_layer"):
        raise exc  # adrc-cosim's layer: the call itself returns fmi2Error with this text
    msg = f"{where}: {type(exc).__name__}: {exc}".replace("%", "%%")
    self.__dict__.setdefault("_cosim_errors", []).append(msg)
    try:
        self.log(msg, Fmi2Status.error)
    except Exception:
        pass


def _cosim_settable(self):
    """value reference -> True for inputs and tunable parameters, False for fixed ones (built
    once per instance: reading pythonfmu's variable properties on every call is slow)."""
    table = self.__dict__.get("_cosim_settable_vrs")
    if table is None or len(table[0]) + len(table[1]) == 0:
        always = set()
        fixed = set()
        for vr, var in self.vars.items():
            if var.causality == Fmi2Causality.input or (
                    var.causality == Fmi2Causality.parameter and var.variability != Fmi2Variability.fixed):
                always.add(vr)
            elif var.causality == Fmi2Causality.parameter:
                fixed.add(vr)
        table = self.__dict__["_cosim_settable_vrs"] = (always, fixed)
    return table


def _cosim_check_set(self, vrs, values):
    always, fixed = _cosim_settable(self)
    initialized = self.__dict__.get("_cosim_initialized", False)
    for vr, value in zip(vrs, values):
        if vr not in always:
            if vr in fixed:
                if initialized:
                    raise ValueError(f"{self.vars[vr].name} is a fixed parameter: set it before "
                                     "initialisation ends")
            elif vr in self.vars:
                raise ValueError(f"{self.vars[vr].name} (value reference {vr}) is not an input or parameter")
            else:
                raise KeyError(f"unknown value reference {vr}")
        if value != value or value in (_INF, -_INF):
            raise ValueError(f"{self.vars[vr].name}: non-finite value {value!r}")


def _cosim_wrap(name, fn):
    if name == "do_step":
        @_functools.wraps(fn)
        def do_step(self, current_time, step_size):
            try:
                errors = self.__dict__.get("_cosim_errors")
                if errors:
                    self.log(f"doStep refused after an earlier error: {errors[-1]}", Fmi2Status.error)
                    return False
                if not (0.0 < step_size < _INF and -_INF < current_time < _INF):  # NaN fails too
                    self.log(f"doStep: expected a finite time and a positive finite step, got "
                             f"t = {current_time!r}, h = {step_size!r}", Fmi2Status.error)
                    return False
                return bool(fn(self, current_time, step_size))
            except Exception as exc:
                _cosim_fail(self, "doStep", exc)
                return False
        return do_step

    @_functools.wraps(fn)
    def guarded(self, *args):
        try:
            if name.startswith("set_"):
                _cosim_check_set(self, *args)
            result = fn(self, *args)
            if name == "exit_initialization_mode":
                self.__dict__["_cosim_initialized"] = True
                self.__dict__.pop("_cosim_rset", None)  # fixed parameters are no longer settable
                self.__dict__.pop("_cosim_rset_last", None)
            return result
        except Exception as exc:
            _cosim_fail(self, name, exc)
            if name in _NAN_OF:
                return [_NAN_OF[name]] * len(args[0]) if args else []
            if name == "_get_fmu_state":
                return {}
            return None
    return guarded


def _cosim_register_variable(self, var, nested=True):
    """pythonfmu's register_variable, noting the variables it gives its default accessors
    (``getattr``/``setattr`` of the attribute of the same name on the slave itself)."""
    own = not (nested and "." in var.name)
    plain_get, plain_set = own and var.getter is None, own and var.setter is None
    _cosim_base_register(self, var, nested)
    d = self.__dict__
    if plain_get:
        d.setdefault("_cosim_plain_get", set()).add(var.value_reference)
    if plain_set and var.setter is not None:
        d.setdefault("_cosim_plain_set", set()).add(var.value_reference)


def _cosim_accessors(self, vrs, setting):
    """How to get (``setting`` False) or set each Real variable of ``vrs`` the fastest way it
    allows: ``("item", container, index)`` for one that declares ``cosim_item = (container,
    index)`` (a vector element whose getter and setter are that subscript), ``("attr", name)``
    for one with pythonfmu's default accessors (the slave's attribute), else ``("call", fn)``
    with its own getter/setter. Raises KeyError for a value reference that is unknown, not
    Real or (setting) not settable now, so that the checked generic path names the problem.
    """
    vars_ = self.vars
    plain = self.__dict__.get("_cosim_plain_set" if setting else "_cosim_plain_get", ())
    if setting:
        always, fixed = _cosim_settable(self)
        initialized = self.__dict__.get("_cosim_initialized", False)
    out = []
    for vr in vrs:
        var = vars_[vr]
        if type(var).__name__ != "Real":
            raise KeyError(vr)
        if setting and (var.setter is None or not (vr in always or (vr in fixed and not initialized))):
            raise KeyError(vr)
        item = getattr(var, "cosim_item", None)
        name = var.local_name
        if item is not None:
            out.append(("item", item[0], int(item[1])))
        elif vr in plain and name.isidentifier() and not _keyword.iskeyword(name):
            out.append(("attr", name))
        else:
            out.append(("call", var.setter if setting else var.getter))
    return out


def _cosim_compile(self, vrs, setting):
    """Compile one function that gets (``setting`` False) or sets the Real variables ``vrs``,
    each the way :func:`_cosim_accessors` says (KeyError as it)."""
    ns = {"_s": self, "_float": float}
    exprs = []
    for k, access in enumerate(_cosim_accessors(self, vrs, setting)):
        if access[0] == "item":
            ns[f"_c{k}"] = access[1]
            exprs.append(f"_c{k}[{access[2]}]")
        elif access[0] == "attr":
            exprs.append(f"_s.{access[1]}")
        else:
            ns[f"_f{k}"] = access[1]
            exprs.append(f"_f{k}" if setting else f"_f{k}()")
    if not setting:
        body = ", ".join(f"_float({e})" for e in exprs)
        return eval(f"lambda: [{body}]", ns)
    lines = [f"    {e}(_v[{k}])" if e.startswith("_f") else f"    {e} = _v[{k}]" for k, e in enumerate(exprs)]
    exec("def _put(_v):\n" + ("\n".join(lines) or "    pass"), ns)
    return ns["_put"]


def _cosim_exchange_function(self, vrs, setting):
    """The compiled get (``setting`` False) or set function of ``vrs``, or None when that set
    cannot take the fast path. Memoised per instance: a host normally exchanges the same
    set every step, so the last one is compared before any other is hashed. (The set
    functions are forgotten when initialisation ends: fixed parameters stop being settable.)"""
    d = self.__dict__
    slot = "_cosim_rset" if setting else "_cosim_rget"
    last = d.get(slot + "_last")
    if last is not None and last[0] == vrs:
        return last[1]
    cache = d.get(slot)
    if cache is None:
        cache = d[slot] = {}
    key = tuple(vrs)
    if key not in cache:
        try:
            cache[key] = _cosim_compile(self, vrs, setting)
        except KeyError:
            cache[key] = None
    fn = cache[key]
    if fn is not None:
        d[slot + "_last"] = (list(vrs), fn)
    return fn


def _cosim_fast_get_real(self, vrs):
    """get_real through the compiled function of the requested set (generic otherwise)."""
    try:
        get = _cosim_exchange_function(self, vrs, False)
        return get() if get is not None else _cosim_generic_get_real(self, vrs)
    except Exception as exc:
        _cosim_fail(self, "get_real", exc)
        return [_NAN_OF["get_real"]] * len(vrs)


def _cosim_fast_set_real(self, vrs, values):
    """set_real: finite values for settable Real variables go straight to their attributes;
    anything else takes the checked path, which refuses the whole call with a message."""
    try:
        s = sum(values)
        if s - s == 0.0:  # every value finite
            put = _cosim_exchange_function(self, vrs, True)
            if put is not None:
                put(values)
                return
        _cosim_check_set(self, vrs, values)
        _cosim_generic_set_real(self, vrs, values)
    except Exception as exc:
        _cosim_fail(self, "set_real", exc)


def _cosim_layer_bindings(self):
    """What adrc-cosim's export layer (cosim/fmi2_export) binds for this slave instead of the
    guarded methods. The layer checks the FMI state, the types, causalities and values and
    the step itself and returns the status on the call, so an error is raised to it
    (``_cosim_fail``), not deferred; ``do_step`` is bound unwrapped and ``exchange(vrs,
    setting)`` gives the compiled get/set function of one set of value references."""
    self.__dict__["_cosim_layer"] = True
    step = type(self).do_step
    step = step.__wrapped__ if getattr(step, "_cosim_guarded", False) else step
    return {"do_step": step.__get__(self, type(self)), "exchange": lambda vrs, setting: _cosim_layer_access(
        self, vrs, setting)}


def _cosim_layer_access(self, vrs, setting):
    """For the layer: per variable of ``vrs``, ``(kind, object, key)`` with kind 0 (attribute
    ``key`` of the slave), 1 (``object[key]``) or 2 (call ``object``), or None when the set
    takes the generic path. The layer reads and writes the values itself, no Python frame."""
    try:
        access = _cosim_accessors(self, vrs, setting)
    except KeyError:
        return None
    out = []
    for a in access:
        if a[0] == "attr":
            out.append((0, self, a[1]))
        elif a[0] == "item":
            out.append((1, a[1], a[2]))
        else:
            out.append((2, a[1], None))
    return tuple(out)


def _cosim_guard_class(cls):
    global _cosim_generic_get_real, _cosim_generic_set_real, _cosim_base_register
    base = next(c for c in cls.__mro__ if c.__name__ == "Fmi2Slave")
    _cosim_generic_get_real, _cosim_generic_set_real = base.get_real, base.set_real
    if cls.register_variable is base.register_variable:
        _cosim_base_register = base.register_variable
        cls.register_variable = _cosim_register_variable
    # not overridden by the slave: the fast paths, which are guarded themselves
    if cls.get_real is base.get_real:
        cls.get_real = _cosim_fast_get_real
        cls.get_real._cosim_guarded = True
    if cls.set_real is base.set_real:
        cls.set_real = _cosim_fast_set_real
        cls.set_real._cosim_guarded = True
    for name in ("do_step",) + _GUARDED:
        fn = getattr(cls, name, None)
        if fn is not None and not getattr(fn, "_cosim_guarded", False):
            wrapped = _cosim_wrap(name, fn)
            wrapped._cosim_guarded = True
            setattr(cls, name, wrapped)
    return cls
