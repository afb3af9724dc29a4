"""The identified plant file: plant.toml with the fitted values written in, each with its
range's reason."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path


from ..config import read_toml
from ..lazy import lazy_module
from ..plant.spec import DOCUMENTED_PLANT_TOML, load_spec
from ..names import Address
from ..points import point_setup
from ..settings import settings_path, shown_path
from .config import IdentifyConfig

pd = lazy_module("pandas", __name__, "pd")


def range_reason(name: str) -> str:
    """The reason its file gives for parameter ``name``'s admissible range (the comment on
    its line in the [ranges] table of plant.toml or of its settings file)."""
    a = Address.parse(name)
    path, key = (DOCUMENTED_PLANT_TOML, a.key) if a.in_plant else (settings_path(a.section), a.key)
    in_ranges = False
    lines = Path(path).read_text().splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^\[ranges\]", line):
            in_ranges = True
        elif line.startswith("["):
            in_ranges = False
        elif in_ranges and re.match(rf"^{key}\s*=", line) and "#" in line:
            parts = [line.split("#", 1)[1].strip()]
            for more in lines[i + 1:]:  # its comment's continuation lines
                if not re.match(r"^\s+#", more):
                    break
                parts.append(more.split("#", 1)[1].strip())
            return " ".join(parts)
    return ""


def _toml_value(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(f"{v:.6g}"))


def identified_plant_text(cfg: IdentifyConfig, params: pd.DataFrame, base) -> str:
    """plant.toml's text with each fitted key's value replaced and a comment saying it was
    identified and from what; the fitted program settings in ``[settings.NAME]`` tables."""
    spec, changes = point_setup(cfg.parameters, list(params.fitted), base)
    fitted = spec.as_dict()
    doc = base.as_dict()
    names = {}
    for f in cfg.parameters:
        if f.address.in_plant:
            names.setdefault((f.address.section, f.address.key), []).append(f.name)
    source = Path(base.source) if Path(base.source).exists() else DOCUMENTED_PLANT_TOML
    lines = source.read_text().splitlines()
    out = [f"# The plant identified by `p5 identify` ({shown_path(cfg.source)}): the documented plant.toml with the fitted",
           "# values of its open parameters (each marked 'identified'), fitted inside their admissible ranges to",
           "# the training statistics alone: " + "; ".join(cfg.training[:2]) + " ... (" + str(len(cfg.training)) +
           " in all, results/identify/train.csv); every other number is a prediction (results/identify/heldout.csv).",
           "# Written by p5 identify: regenerate it rather than editing it."]
    section = None
    for line in lines:
        m = re.match(r"^\[(\w+)\]\s*$", line)
        if m:
            section = m.group(1)
        k = re.match(r"^(\w+)(\s*=\s*)(\[[^\]]*\]|[^#\s]+)(\s*)(#.*)?$", line)
        if k and section and (section, k.group(1)) in names and section in fitted:
            key = k.group(1)
            value = fitted[section][key]
            bounds = "; ".join(c for c in params[params.name.isin(names[(section, key)])].comment if c)
            comment = (f"# identified (from the training set): was {_toml_value(doc[section][key])}; "
                       + (f"{bounds}; " if bounds else "") + (k.group(5) or "").lstrip("# "))
            line = f"{key}{k.group(2)}{_toml_value(value)}   {comment}".rstrip()
        out.append(line)
    if changes:
        out.append("")
        out.append("# The program's open settings, identified with the plant (they override the settings files'")
        out.append("# values when this plant runs without an explicit --settings file).")
        for name, keys in changes.items():
            out.append(f"[settings.{name}]")
            for key, value in keys.items():
                was = read_toml(settings_path(name), "settings")[key]
                bounds = "".join(params[params.name == f"settings.{name}.{key}"].comment)
                out.append(f"{key} = {_toml_value(value)}   # identified (from the training set): {name}.toml has "
                           f"{_toml_value(was)}" + (f"; {bounds}" if bounds else ""))
    return "\n".join(out) + "\n"


def carry_fit(cfg: IdentifyConfig, out: Path, base, plant_out: Path | None = None) -> str:
    """The identified plant file again, without a fit: the fitted values of ``out``'s
    parameters.csv written into plant ``base`` (the documented plant as it is now).  For a
    plant change that adds a parameter the committed fit has not seen: every key the fit
    did not have keeps ``base``'s documented value, and the file's header says the values
    were carried, not fitted on this plant.  Returns the text (also into ``out`` and
    ``plant_out``); refuses a parameters.csv whose parameters are not ``cfg``'s."""
    params = pd.read_csv(Path(out) / "parameters.csv")
    known = {f.name: f for f in cfg.parameters}
    unknown = [n for n in params.name if n not in known]
    if unknown:
        raise ValueError(f"{out}/parameters.csv holds parameters {shown_path(cfg.source)} does not: "
                         f"{', '.join(unknown)}; run p5 identify to fit them")
    # the fit's parameters, in its order; one the file added since keeps its documented value
    man = Path(out) / "manifest.json"
    training = json.loads(man.read_text())["training"] if man.exists() else cfg.training  # the set it was fitted to
    fit = dataclasses.replace(cfg, parameters=tuple(known[n] for n in params.name), training=tuple(training))
    params["comment"] = params["comment"].astype(object).fillna("")
    params["fitted"] = [f.value(v) for f, v in zip(fit.parameters, params.fitted)]
    text = identified_plant_text(fit, params, base)
    mark = "# Written by p5 identify"
    text = text.replace(mark, "# Carried: the committed fit's values written into the documented plant as it is now, "
                        "without a new fit;\n# every key that fit did not have keeps its documented value (p5 identify "
                        "--rewrite-plant).\n" + mark, 1)
    (Path(out) / "plant-identified.toml").write_text(text)
    load_spec(Path(out) / "plant-identified.toml")  # a valid plant
    if plant_out is not None:
        Path(plant_out).write_text(text)
    return text
