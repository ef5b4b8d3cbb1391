"""Writing SSP 1.0 system files: a ``SystemStructure.ssd`` and, packed with its FMUs, an ``.ssp`` archive.

Used by ``build.py`` for the crane system and by the tests for small systems. The archives are reproducible:
entries in a fixed order with a fixed timestamp, so the same inputs give the same bytes.
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

from master.system_structure import NAMESPACES, ssp_type_name

FIXED_ZIP_TIME = (1980, 1, 1, 0, 0, 0)
SSC_TYPES = ("Real", "Integer", "Boolean", "String")
# Every inline parameter set gets this name: ecos applies the sets of one name, chosen at its init
# (``EcosSimulation.init(parameter_set="initial")``); libcosim and this master apply them all.
PARAMETER_SET_NAME = "initial"


def connectors_of_fmu(fmu: Path) -> list[tuple[str, str, str]]:
    """The (name, kind, type) of every input, output and parameter of an FMI 2.0 or 3.0 FMU, in its variable
    order, with the SSP type names (an FMI 3.0 Float64 is Real, an Int32 Integer); variables of FMI 3.0 types
    SSP has no name for (Float32, Int64...) are left out.

    SSP tools such as libcosim require each connected variable to be declared as a connector of its
    component; declaring all of them also documents the component's interface in the SSD.
    """
    from fmpy import read_model_description

    connectors = []
    for variable in read_model_description(str(fmu)).modelVariables:
        type_name = ssp_type_name(variable.type)
        if variable.causality in ("input", "output", "parameter") and type_name in SSC_TYPES:
            connectors.append((variable.name, variable.causality, type_name))
    return connectors


def system_structure_xml(
    name: str,
    components: Mapping[str, str],
    connections: Iterable[tuple[str, str]],
    parameters: Mapping[str, Mapping[str, float | int | bool | str]] | None = None,
    stop_time: float | None = None,
    connectors: Mapping[str, list[tuple[str, str, str]]] | None = None,
) -> str:
    """The text of a SystemStructure.ssd.

    ``components`` maps a component name to its FMU source (a path relative to the .ssd, for example
    ``resources/CraneHydraulics.fmu``), in the order the components are to be written (the master's default
    Gauss-Seidel order). ``connections`` are ``("a.output", "b.input")`` pairs. ``parameters`` maps a
    component to inline start values (written as ``ssv:ParameterSet``). ``connectors`` maps a component to
    its connectors as (name, kind, type), see :func:`connectors_of_fmu`.
    """
    parameters = parameters or {}
    connectors = connectors or {}
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssd:SystemStructureDescription xmlns:ssd="{NAMESPACES["ssd"]}" xmlns:ssc="{NAMESPACES["ssc"]}"'
        f' xmlns:ssv="{NAMESPACES["ssv"]}" version="1.0" name={quoteattr(name)}>',
        f"  <ssd:System name={quoteattr(name)}>",
        "    <ssd:Elements>",
    ]
    for component, source in components.items():
        lines.append(
            f'      <ssd:Component name={quoteattr(component)} type="application/x-fmu-sharedlibrary"'
            f" source={quoteattr(source)}>"
        )
        if connectors.get(component):
            lines.append("        <ssd:Connectors>")
            for connector, kind, type_name in connectors[component]:
                lines.append(
                    f"          <ssd:Connector name={quoteattr(connector)} kind={quoteattr(kind)}>"
                    f"<ssc:{type_name}/></ssd:Connector>"
                )
            lines.append("        </ssd:Connectors>")
        values = parameters.get(component, {})
        if values:
            lines += [
                "        <ssd:ParameterBindings>",
                "          <ssd:ParameterBinding>",
                "            <ssd:ParameterValues>",
                f'              <ssv:ParameterSet version="1.0" name="{PARAMETER_SET_NAME}">',
                "                <ssv:Parameters>",
            ]
            for variable, value in values.items():
                type_name, text = _typed(value)
                lines.append(
                    f"                  <ssv:Parameter name={quoteattr(variable)}>"
                    f"<ssv:{type_name} value={quoteattr(text)}/></ssv:Parameter>"
                )
            lines += [
                "                </ssv:Parameters>",
                "              </ssv:ParameterSet>",
                "            </ssd:ParameterValues>",
                "          </ssd:ParameterBinding>",
                "        </ssd:ParameterBindings>",
            ]
        lines.append("      </ssd:Component>")
    connections = list(connections)
    lines.append("    </ssd:Elements>")
    if connections:  # the schema wants at least one Connection in a Connections element
        lines.append("    <ssd:Connections>")
    for start, end in connections:
        start_element, start_connector = start.split(".", 1)
        end_element, end_connector = end.split(".", 1)
        lines.append(
            f"      <ssd:Connection startElement={quoteattr(start_element)} "
            f"startConnector={quoteattr(start_connector)} endElement={quoteattr(end_element)} "
            f"endConnector={quoteattr(end_connector)}/>"
        )
    if connections:
        lines.append("    </ssd:Connections>")
    lines.append("  </ssd:System>")
    if stop_time is not None:
        lines.append(f'  <ssd:DefaultExperiment startTime="0" stopTime="{stop_time!r}"/>')
    lines.append("</ssd:SystemStructureDescription>")
    return "\n".join(lines) + "\n"


def _typed(value: float | int | bool | str) -> tuple[str, str]:
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    if isinstance(value, float):
        return "Real", repr(value)
    return "String", str(value)


def write_ssp(path: Path, ssd_text: str, resources: Mapping[str, Path]) -> Path:
    """Pack ``SystemStructure.ssd`` and ``resources`` (archive name -> file) into a reproducible .ssp."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp")
    with zipfile.ZipFile(temporary, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        entries = [("SystemStructure.ssd", ssd_text.encode("utf-8"))]
        entries += [(name, Path(file).read_bytes()) for name, file in sorted(resources.items())]
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, data)
    temporary.replace(path)
    return path
