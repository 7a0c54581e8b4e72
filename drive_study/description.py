"""What an FMU's modelDescription.xml declares, read from the .fmu with the standard library
only (so that the SSP builder runs without the .venv): variables and selector codes."""
import xml.etree.ElementTree as ET
import zipfile


def read_description(fmu_path):
    """The root element of the FMU's modelDescription.xml."""
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def read_variables(fmu_path):
    """name -> (type, causality, start) from an FMI 2.0 modelDescription.xml."""
    out = {}
    for sv in read_description(fmu_path).iter("ScalarVariable"):
        kind = next(iter(sv))
        out[sv.get("name")] = (kind.tag, sv.get("causality", "local"), kind.get("start"))
    return out


def read_selectors(fmu_path):
    """{variable: {item name: code}} of the Selector vendor annotations (e.g. ntf_design)."""
    out = {}
    for sel in read_description(fmu_path).iter("Selector"):
        out[sel.get("variable")] = {item.get("name"): int(item.get("value")) for item in sel.iter("Item")}
    return out
