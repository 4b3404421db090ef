import egm_py


def test_module_imports_and_has_version():
    assert egm_py.__version__.count(".") == 2
