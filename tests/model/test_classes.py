import pytest

from model.classes import (
    CLASSES,
    NUM_PARTS,
    UnknownClassError,
    label_rgb,
    parse_class_names,
    parse_class_values,
    part_id,
    resolve_class,
)


def test_order_and_parts():
    assert [c.name for c in CLASSES] == ["bottle", "eyeglasses", "headphones", "knife", "mug", "scissors"]
    assert NUM_PARTS == 12
    assert part_id(4, 1) == 9 and part_id(0, 0) == 0


@pytest.mark.parametrize("value,expected", [(4, "mug"), ("4", "mug"), ("MuG", "mug"), (" knife ", "knife"), (0, "bottle")])
def test_resolve(value, expected):
    assert resolve_class(value).name == expected


@pytest.mark.parametrize("value", [-1, 6, 10**9, "1e9", "../../etc", "", "cup", True, "¹", "٣", "²4"])
def test_resolve_rejects(value):
    with pytest.raises(UnknownClassError):
        resolve_class(value)


def test_colours_red_and_yellow():
    assert label_rgb(1)[0] > 200 and label_rgb(1)[1] < 100
    assert label_rgb(0)[0] > 200 and label_rgb(0)[1] > 150


def test_per_class_values_are_read_by_name_or_id_and_a_bare_name_is_refused():
    assert parse_class_values(" Mug=1, 0=0.5,", "OFFSET") == {"mug": 1.0, "bottle": 0.5}
    with pytest.raises(ValueError, match="'knife' is not NAME=WEIGHT"):
        parse_class_values("knife", "WEIGHT")
    with pytest.raises(ValueError, match="unknown class"):
        parse_class_values("cup=1", "OFFSET")


def test_class_lists_are_read_by_name_or_id_in_order_each_once():
    assert parse_class_names("knife, 4,Knife") == ["knife", "mug"] and parse_class_names("") == []
    with pytest.raises(UnknownClassError, match="cup"):
        parse_class_names("mug,cup")
