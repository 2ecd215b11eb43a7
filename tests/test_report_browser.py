"""report.html of a ``--quick`` study in a real browser, headless Chromium (issue 16): every
image loads, nothing fails to load or logs an error, and the first screen holds the answer.

Skips, saying so, where Chromium is not installed (Debian: ``apt-get install chromium``). The
screenshot of the first screen is kept in ``.ci/artifacts/report_first_screen.png``.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--window-size=1280,900", "--virtual-time-budget=10000",
]  # fmt: skip

# injected into a copy of the report: records failed loads and console errors from the first
# byte, then every image's natural width and where the answer section starts
PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(e.target && e.target !== window
  ? 'failed to load ' + (e.target.src || e.target.href) : String(e.message)), true);
const origError = console.error;
console.error = (...a) => { window.__errors.push(a.join(' ')); origError(...a); };
window.addEventListener('load', () => {
  const a = document.getElementById('answer');
  const out = {images: [...document.images].map(i => [i.getAttribute('src'), i.naturalWidth]),
               errors: window.__errors, answerTop: a ? a.getBoundingClientRect().top : null,
               answerText: a ? a.parentElement.innerText.slice(0, 4000) : '',
               height: window.innerHeight};
  const pre = document.createElement('pre'); pre.id = 'vexatlab-probe';
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});
</script>"""

pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium): the "
    "headless-browser check of report.html is skipped"
)


def _chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", *args],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def test_report_in_headless_chromium(tmp_path, kirsch_quick_dir):
    study = tmp_path / "study"
    shutil.copytree(kirsch_quick_dir, study)
    html = (study / "report.html").read_text()
    probe = study / "_probe.html"
    probe.write_text(html.replace("<head>", "<head>" + PROBE, 1))
    res = _chromium(tmp_path, "--dump-dom", probe.as_uri())
    m = re.search(r'<pre id="vexatlab-probe">(.*?)</pre>', res.stdout, re.S)
    assert m, f"no probe output (exit {res.returncode}): {res.stderr[-2000:]}"
    found = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&")
                       .replace("&lt;", "<").replace("&gt;", ">"))  # fmt: skip
    n_images = len(re.findall(r"<img ", html))
    assert len(found["images"]) == n_images >= 5
    assert all(width > 0 for _, width in found["images"]), found["images"]
    assert found["errors"] == []
    # the answer starts on the first screen, with the ranking and the paper-comparison count
    assert found["answerTop"] is not None and found["answerTop"] < found["height"]
    assert "closest to the cat soleus" in found["answerText"]
    assert "within tolerance" in found["answerText"]
    shot = ROOT / ".ci" / "artifacts" / "report_first_screen.png"
    shot.parent.mkdir(parents=True, exist_ok=True)
    res = _chromium(tmp_path, f"--screenshot={shot}", (study / "report.html").as_uri())
    assert shot.is_file() and shot.stat().st_size > 10_000, res.stderr[-2000:]
