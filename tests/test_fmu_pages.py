"""The FMUs' documentation pages: a contents list, then "Use" (starting on the reference first), then the theory."""

import zipfile

import lxml.html
import numpy as np
import pytest
from iiwa import IIWA

from ilc_fmi.fmu.controller import documentation, native_build
from ilc_fmi.fmu.plant.documentation import SECTIONS as PLANT_SECTIONS
from ilc_fmi.fmu.plant.documentation import documentation_html
from ilc_fmi.task.reference_file import read_reference


def check_contents_then_use(page, sections):
    """The page opens with a contents list linking every section, in page order, and "Use" comes first."""
    tree = lxml.html.document_fromstring(page)
    nav = tree.find(".//nav")
    assert nav is not None and nav.getprevious().tag == "p"  # right after the introduction
    links = [a.get("href") for a in nav.iter("a")]
    assert links == [f"#{anchor}" for anchor, _, _ in sections]
    in_page = [h.get("id") for h in tree.iter("h2", "h3") if h.get("id")]
    assert in_page == [anchor for anchor, _, _ in sections]  # every link lands, and in the listed order
    headings = [h.text_content() for h in tree.iter("h2")]
    assert headings[:2] == ["Contents", "Use"]
    return tree


@pytest.fixture(scope="module")
def controller_pages(controller_fmu, controller_reference):
    with zipfile.ZipFile(controller_fmu) as z:
        python = z.read("documentation/index.html").decode()
    native = native_build.generate_files(IIWA, controller_reference, ("linux64",))["documentation/index.html"].decode()
    return {"python": python, "native": native}


@pytest.mark.parametrize("kind", ["python", "native"])
def test_controller_pages_open_with_the_reference_start(controller_pages, controller_reference, kind):
    tree = check_contents_then_use(controller_pages[kind], documentation.SECTIONS)
    start = tree.get_element_by_id("start")
    table = start.getnext().getnext()
    assert table.tag == "table"
    rows = [[cell.text_content() for cell in row] for row in table.iter("tr")][1:]
    reference = read_reference(controller_reference)
    shown = np.array([[float(r[1]), float(r[3])] for r in rows])
    np.testing.assert_allclose(shown[:, 0], reference.q_d[0], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(shown[:, 1], reference.qd_d[0], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose([float(r[2]) for r in rows], np.degrees(reference.q_d[0]), atol=1e-4)
    assert "ilc-fmi show SCENARIO" in table.getnext().text_content()  # where a scenario's settled start is


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_plant_page_opens_with_use(fmi_version):
    tree = check_contents_then_use(documentation_html(IIWA, fmi_version), PLANT_SECTIONS)
    use = tree.get_element_by_id("use")
    assert use.getnext().get("id") == "start" and "q0" in use.getnext().getnext().text_content()
