"""The CLI's value parser: numbers, START:STOP:NUM ranges and comma lists."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from jaxpend.cli._model_flags import parse_values
from jaxpend.cli._usage_error import UsageError

finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e12, max_value=1e12)


@given(start=finite, stop=finite, num=st.integers(min_value=1, max_value=500))
def test_range_is_inclusive_linspace(start, stop, num):
    values = parse_values(f"{start!r}:{stop!r}:{num}", "--A")
    np.testing.assert_array_equal(values, np.linspace(start, stop, num))


@given(st.lists(finite, min_size=1, max_size=20))
def test_comma_list_round_trips(numbers):
    values = parse_values(",".join(repr(x) for x in numbers), "--A")
    np.testing.assert_array_equal(values, numbers)


@given(num=st.integers(max_value=0))
def test_range_with_num_below_one_is_refused(num):
    with pytest.raises(UsageError, match=r"--A: NUM must be an integer >= 1"):
        parse_values(f"0:1:{num}", "--A")


@given(st.text(alphabet="abcxyz!@ ", min_size=1, max_size=8).filter(lambda s: s.strip()))
def test_non_numbers_are_refused_naming_the_flag(junk):
    with pytest.raises(UsageError, match="--omega"):
        parse_values(f"1:{junk}:3", "--omega")
    with pytest.raises(UsageError, match="--omega"):
        parse_values(f"1,{junk}", "--omega")


@pytest.mark.parametrize(
    "text", ["nan", "inf", "1:-inf:3", "1,nan", "", "1,,2", "1:2", "1:2:3:4", "0:1:2.5"]
)
def test_malformed_values_are_refused(text):
    with pytest.raises(UsageError):
        parse_values(text, "--A")


def test_single_number():
    assert parse_values(" 1.5 ", "--A").tolist() == [1.5]
    assert math.isclose(parse_values("2e-3", "--A")[0], 2e-3)
