"""Screenshots of MLflow's UI in headless Chromium (for the docs).

    python -m spap.tools.ui_screenshot --uri sqlite:///outputs/mlflow.db --out docs/images \
        --run RUN_ID --compare RUN_ID,RUN_ID,RUN_ID [--wait-s 25]

Starts ``mlflow ui`` on 127.0.0.1 (one worker, no job executor) over the store, opens the run's page and
the runs' comparison in Debian's headless Chromium (``apt-get install chromium``, with the flags this
machine's closed network needs) driven over the DevTools protocol, saves ``mlflow_run.png`` and
``mlflow_compare.png``, and stops the UI.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]
# [s] ours: MLflow's single-page app has fetched the runs and drawn its charts by then
WAIT_S = 15.0
WIDTH_PX = 1600  # [px] ours: wide enough for the run page's tags and the comparison's columns
# [px] ours: tall enough for the params / metrics tables
RUN_HEIGHT_PX, COMPARE_HEIGHT_PX = (1500, 1900)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start_ui(uri: str, port: int) -> subprocess.Popen:
    """``mlflow ui`` on 127.0.0.1:port over the store at ``uri``, once it answers /health."""
    mlflow = str(Path(sys.executable).parent / "mlflow")
    server = subprocess.Popen(
        [
            mlflow,
            "ui",
            "--backend-store-uri",
            uri,
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
        ],
        env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while True:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=2)
            return server
        except OSError as exc:
            if server.poll() is not None or time.monotonic() > deadline:
                stop_ui(server)
                raise RuntimeError("mlflow ui did not start") from exc
            time.sleep(0.3)


def stop_ui(server: subprocess.Popen) -> None:
    try:
        os.killpg(server.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    server.wait(timeout=30)


# Run in the page once it has loaded: close MLflow's assistant panel (it opens itself on a first visit) and
# turn on the comparison's "Show diff only" switches (only what differs between the runs).
PAGE_SETUP_JS = """(() => {
  const b = document.querySelector('[data-component-id="mlflow.assistant.chat_panel.close"]');
  if (b) { b.click(); }
  document.querySelectorAll('[role="switch"]').forEach(s => {
    if (s.getAttribute('aria-checked') !== 'true') s.click(); });
  return true; })()"""


def shoot(url: str, out: Path, height_px: int, wait_s: float = WAIT_S) -> None:
    """A PNG of ``url`` as headless Chromium draws it ``wait_s`` after loading, the assistant panel closed
    (driven over the DevTools protocol with aiohttp, which MLflow brings)."""
    import asyncio

    out.parent.mkdir(parents=True, exist_ok=True)
    profile = out.parent / f".chromium-{os.getpid()}"
    port = free_port()
    width, height = WIDTH_PX, height_px
    browser = subprocess.Popen(
        [
            CHROMIUM,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--remote-debugging-port={port}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        png = asyncio.run(_cdp_screenshot(port, url, width, height, wait_s))
        out.write_bytes(png)
    finally:
        os.killpg(browser.pid, signal.SIGTERM)
        browser.wait(timeout=30)
        subprocess.run(["rm", "-rf", str(profile)], check=False)


async def _cdp_screenshot(port: int, url: str, width: int, height: int, wait_s: float) -> bytes:
    import asyncio
    import base64

    import aiohttp

    async with aiohttp.ClientSession() as http:
        deadline = time.monotonic() + 60
        while True:
            try:
                async with http.get(f"http://127.0.0.1:{port}/json/list") as response:
                    pages = [t for t in await response.json() if t["type"] == "page"]
                if pages:
                    break
            except aiohttp.ClientError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("headless Chromium did not open its DevTools port")
            await asyncio.sleep(0.3)
        async with http.ws_connect(pages[0]["webSocketDebuggerUrl"], max_msg_size=0) as ws:
            counter = 0

            async def send(method: str, **params: object) -> dict:
                nonlocal counter
                counter += 1
                await ws.send_json({"id": counter, "method": method, "params": params})
                while True:
                    message = await ws.receive_json()
                    if message.get("id") == counter:
                        return message.get("result", {})

            await send(
                "Emulation.setDeviceMetricsOverride",
                width=width,
                height=height,
                deviceScaleFactor=1,
                mobile=False,
            )
            await send("Page.navigate", url=url)
            await asyncio.sleep(wait_s)
            await send("Runtime.evaluate", expression=PAGE_SETUP_JS)
            await asyncio.sleep(2.0)
            shot = await send("Page.captureScreenshot", format="png")
            return base64.b64decode(shot["data"])


def experiment_of(base: str, run_id: str) -> str:
    with urllib.request.urlopen(
        f"{base}/api/2.0/mlflow/runs/get?run_id={run_id}", timeout=30
    ) as response:
        return json.loads(response.read())["run"]["info"]["experiment_id"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uri", required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--run", required=True, help="the run whose page is shot")
    parser.add_argument(
        "--compare", required=True, help="comma-separated run ids compared in one view"
    )
    parser.add_argument("--wait-s", type=float, default=WAIT_S)
    args = parser.parse_args()
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    server = start_ui(args.uri, port)
    try:
        run_experiment = experiment_of(base, args.run)
        shoot(
            f"{base}/#/experiments/{run_experiment}/runs/{args.run}?workflowType=machine_learning",
            args.out / "mlflow_run.png",
            RUN_HEIGHT_PX,
            args.wait_s,
        )
        ids = args.compare.split(",")
        experiments = sorted({experiment_of(base, i) for i in ids})
        query = urllib.parse.urlencode(
            {
                "runs": json.dumps(ids),
                "experiments": json.dumps(experiments),
                "workflowType": "machine_learning",
            }
        )
        shoot(
            f"{base}/#/compare-runs?{query}",
            args.out / "mlflow_compare.png",
            COMPARE_HEIGHT_PX,
            args.wait_s,
        )
    finally:
        stop_ui(server)
    print(f"wrote {args.out / 'mlflow_run.png'} and {args.out / 'mlflow_compare.png'}")


if __name__ == "__main__":
    main()
