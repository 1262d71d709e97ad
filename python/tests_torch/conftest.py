# The fixtures of python/tests (repo_root, glide_binary), shared, and its
# modules importable (test_onnx's bound).
import importlib.util
import pathlib
import sys

TESTS = pathlib.Path(__file__).resolve().parents[1] / "tests"
sys.path.insert(0, str(TESTS))
_spec = importlib.util.spec_from_file_location("glide_tests_conftest", TESTS / "conftest.py")
_shared = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_shared)
glide_binary, repo_root = _shared.glide_binary, _shared.repo_root
