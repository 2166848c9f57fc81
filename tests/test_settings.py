"""The status vocabularies: members are their words wherever a word was used."""

import json

import pytest

from planner.settings import DemoVerdict, IKStatus, PlacementStatus, ReplayStatus, TargetVerdict

VOCABULARIES = [DemoVerdict, IKStatus, PlacementStatus, ReplayStatus, TargetVerdict]


@pytest.mark.parametrize("vocabulary", VOCABULARIES)
def test_members_are_their_words(vocabulary):
    for member in vocabulary:
        word = member.value
        assert member == word and hash(member) == hash(word)
        assert str(member) == word and f"{member}" == word and f"{member:>20}" == f"{word:>20}"
        assert json.dumps({"status": member}) == json.dumps({"status": word})
        assert {word: 1}[member] == 1 and member in {word}
        assert vocabulary(word) is member
    assert vocabulary.words() == tuple(m.value for m in vocabulary)
    assert len(set(vocabulary.words())) == len(vocabulary)
