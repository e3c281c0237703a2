"""The presses of a latched stop: each console withdraws its own, a press in nobody's name only
the host clears, and a flood of E-stops from the network stays bounded and short to describe."""

from __future__ import annotations

from transport.service.stop_latch import MAX_PRESSES, OVERFLOW, StopLatch, describe

A, B = "a" * 32, "b" * 32


def test_each_console_withdraws_its_own_presses_and_nobody_elses() -> None:
    latch = StopLatch()
    latch.press("E-stop by console 'a'", A, "a")
    latch.press("fault force_limit", "", "")  # nobody held the lease
    latch.press("E-stop by console 'b'", B, "b")
    mine, others = latch.split(A)
    assert [p.cause for p in mine] == ["E-stop by console 'a'"]
    assert [p.owner() for p in others] == ["the controller's host only", "console 'b'"]
    assert latch.split("")[0] == () and latch.split("c" * 32)[0] == ()
    generation = latch.generation()
    assert latch.withdraw(A) == 1 and latch.withdraw(A) == 0
    assert latch.generation() == generation + 1
    assert latch.withdraw(B) == 1 and latch.latched()  # the press in nobody's name stays
    assert not latch.press_if_clear("fault estop")  # explained by what is pressed already
    latch.clear()
    assert not latch.latched() and latch.press_if_clear("fault estop")


def test_a_flood_of_estops_stays_bounded_and_short_to_describe() -> None:
    latch = StopLatch()
    for i in range(10 * MAX_PRESSES):
        latch.press(f"E-stop by console '{'x' * 60}{i}'", f"{i:032d}", f"{'x' * 60}{i}")
        latch.press("E-stop by console 'same'")  # repeated: kept once
    presses = latch.presses()
    assert len(presses) == MAX_PRESSES + 1 and presses[-1].cause == OVERFLOW
    assert presses[-1].owner() == "the controller's host only"
    text = describe(presses)
    assert len(text) < 1000 and text.endswith(f"; and {MAX_PRESSES - 2} more")
