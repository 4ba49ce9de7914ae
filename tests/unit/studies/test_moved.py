"""The recognition study moved to goalbayes.studies; the old module still imports, with a
warning naming the new one."""

import importlib
import sys

import pytest


def test_recognition_study_shim_warns_and_names_the_new_module():
    sys.modules.pop("goalbayes.recognition_study", None)
    with pytest.warns(DeprecationWarning, match=r"goalbayes\.studies\.recognition"):
        old = importlib.import_module("goalbayes.recognition_study")
    new = importlib.import_module("goalbayes.studies.recognition")
    assert old.RecognitionConfig is new.RecognitionConfig and old.METHOD is new.METHOD
