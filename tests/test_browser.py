"""The documentation as a person sees it: each FMU's page (both FMI versions, from the packaged
archives in dist/) and the documentation site's pages (target/site/, `scripts/docs`), rendered in
headless Chromium (Debian's `chromium`) at 1280 × 800. Checked, as a reader would: every image
loads, nothing scrolls sideways, and on an FMU page the first screen shows the title, the icon
with its ports and the whole quick-start example, and the FMI 3.0 page names no FMI 2.0
function or status. A script added to a copy of the page
measures it after the load event and writes its findings into the DOM that `--dump-dom` prints.
The screenshots go to target/screenshots/ (never into the repository).
"""
import json
import re
import shutil
import subprocess
import zipfile

import pytest

from drive_study.fmu import ROOT, fmu_file, fmu_names

CHROMIUM = shutil.which("chromium")
WIDTH, HEIGHT = 1280, 800
SHOTS = ROOT / "target" / "screenshots"

MEASURE = """<script>
window.addEventListener('load', () => {
  const box = e => e ? e.getBoundingClientRect() : null;
  const quick = [...document.querySelectorAll('h2')].find(h => h.textContent.trim() === 'Quick start');
  let code = quick;
  while (code && code.tagName !== 'PRE') code = code.nextElementSibling;
  const bottom = e => (box(e) ? box(e).bottom : null);
  const out = {
    images: [...document.images].map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0]),
    overflow: document.documentElement.scrollWidth - document.documentElement.clientWidth,
    height: window.innerHeight,
    title: bottom(document.querySelector('h1')),
    icon: bottom(document.querySelector('img.ports')),
    quick: bottom(code),
  };
  const p = document.createElement('pre');
  p.id = '__measured';
  p.textContent = JSON.stringify(out);
  document.body.appendChild(p);
});
</script>"""


def chromium(*args):
    if CHROMIUM is None:
        pytest.fail("chromium is not installed (scripts/setup installs Debian's chromium)", pytrace=False)
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=10000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def measure(page, shot):
    """Renders `page` (an .html file whose relative links resolve beside it): its measurements
    and a screenshot at `shot`."""
    copy = page.with_name("__measured_" + page.name)
    copy.write_text(page.read_text(encoding="utf-8").replace("</body>", MEASURE + "</body>"), encoding="utf-8")
    try:
        run = chromium("--dump-dom", copy.as_uri())
        m = re.search(r'<pre id="__measured">(.*?)</pre>', run.stdout, re.S)
        assert m, f"{page}: no measurement (chromium: {run.stderr[-400:]})"
        shot.parent.mkdir(parents=True, exist_ok=True)
        chromium(f"--screenshot={shot}", page.as_uri())
        return json.loads(m.group(1))
    finally:
        copy.unlink()


def fmu_pages(tmp):
    """(id, index.html) of each FMU's page, both versions, extracted with its images."""
    out = []
    for name in fmu_names():
        for fmi3 in (False, True):
            path = fmu_file(name, fmi3=fmi3)
            if not path.exists():
                pytest.fail(f"{path} missing: run scripts/build-fmus", pytrace=False)
            d = tmp / name / ("fmi3" if fmi3 else "fmi2")
            with zipfile.ZipFile(path) as z:
                z.extractall(d, [n for n in z.namelist() if n.startswith("documentation/")])
            out.append((f"{name}-{'fmi3' if fmi3 else 'fmi2'}", d / "documentation" / "index.html"))
    return out


@pytest.fixture(scope="module")
def fmu_measurements(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pages")
    out = {}
    for key, page in fmu_pages(tmp):
        out[key] = measure(page, SHOTS / "fmus" / f"{key}.png")
        out[key]["fmi2_names"] = sorted(set(re.findall(r"fmi2[A-Z]\w*", page.read_text(encoding="utf-8"))))
    return out


@pytest.mark.parametrize("name", fmu_names())
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_an_fmu_page_shows_title_icon_and_quick_start_on_its_first_screen(fmu_measurements, name, version):
    m = fmu_measurements[f"{name}-{version}"]
    broken = [src for src, ok in m["images"] if not ok]
    assert not broken, f"{name} {version}: broken images {broken}"
    assert len(m["images"]) >= 2, f"{name} {version}: the ports image and at least one figure, got {m['images']}"
    assert m["overflow"] <= 0, f"{name} {version}: {m['overflow']} px of horizontal overflow at {WIDTH} px"
    if version == "fmi3":
        assert not m["fmi2_names"], f"{name}: the FMI 3.0 page speaks FMI 2.0: {m['fmi2_names']}"
    for part in ("title", "icon", "quick"):
        assert m[part] is not None, f"{name} {version}: no {part} on the page"
        assert m[part] <= m["height"], f"{name} {version}: the {part} ends at {m[part]:.0f} px, below the first screen ({m['height']} px)"


SITE = ROOT / "target" / "site"
#: the site's pages a newcomer opens first: the index, an FMU's packaged page as the site serves
#: it (both versions), the studies' overview and Table V's page with its figure
SITE_PAGES = ("index.html", "fmus.html", "fmus/VectorDeltaSigmaModulator/fmi2/documentation/index.html",
              "fmus/VectorDeltaSigmaModulator/fmi3/documentation/index.html", "studies/index.html",
              "studies/vector.html")


@pytest.fixture(scope="module")
def site():
    """The site as scripts/docs builds it (in a fresh build, from dist/ and results/)."""
    run = subprocess.run([str(ROOT / "scripts" / "docs"), "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, f"scripts/docs failed:\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    return SITE


@pytest.mark.parametrize("page", SITE_PAGES)
def test_a_site_page_renders_without_broken_images_or_sideways_scrolling(site, page):
    m = measure(site / page, SHOTS / "site" / (page.replace("/", "_").replace(".html", ".png")))
    broken = [src for src, ok in m["images"] if not ok]
    assert not broken, f"{page}: broken images {broken}"
    assert m["overflow"] <= 0, f"{page}: {m['overflow']} px of horizontal overflow at {WIDTH} px"
    assert m["title"] is not None and m["title"] <= m["height"], f"{page}: no title on the first screen"
