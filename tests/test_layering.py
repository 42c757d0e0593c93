import subprocess
import sys

MODULES = [
    "latte", "latte.geometry", "latte.calibration", "latte.dataset", "latte.ground", "latte.oneclick",
    "latte.annotation", "latte.store", "latte.synthetic", "latte.labels.classes", "latte.labels.kitti",
    "latte.cli",
]


def test_latte_never_imports_flask():
    code = "import sys\n" + "".join(f"import {m}\n" for m in MODULES) + "print('flask' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_cli_help_works_without_starting_anything():
    out = subprocess.run([sys.executable, "-m", "latte", "serve", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "--annotations" in out.stdout and "127.0.0.1" in out.stdout


def test_the_app_starts_without_torch(synthetic_root):
    """torch and torchvision (seconds to import) load when a model is first asked for, not at start-up."""
    code = ("import sys\nfrom app import create_app\n"
            f"create_app({{'DATA_DIR': {str(synthetic_root)!r}, 'ANNOTATIONS_DIR': '/nonexistent'}})\n"
            "print('torch' in sys.modules, 'torchvision' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False False"
