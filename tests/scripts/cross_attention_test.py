#!/usr/bin/env python3
"""The cooperative block's cross-attention (scripts/pytorch_twin.py, which the C++ network equals
to 1e-4 in pytorch_twin_tests) reads every other person's keys gathered per person. Here it is
checked against the plain formulation it replaces: one softmax per query over every person's
keys, the querying person's own keys and the invalid ones masked out. Two and three people, with
padding, invalid memory and a person whose every other person is padded at a frame."""
import os
import sys
import unittest

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(sys.argv[1]))
import pytorch_twin as twin  # noqa: E402


def masked_cross_attention(attention, query, source, valid):
    """query, source [B, P, L, d]; valid [B, P, L]: for each query of person p, softmax over the
    keys of persons other than p that are valid; zero where there are none."""
    B, P, L, d = source.shape
    H = attention.heads
    dh = d // H
    keys = attention.k(source).reshape(B, P * L, H, dh).permute(0, 2, 1, 3)       # [B, H, P L, dh]
    values = attention.v(source).reshape(B, P * L, H, dh).permute(0, 2, 1, 3)
    out = torch.zeros(B, P, L, d)
    person_of_key = torch.arange(P).repeat_interleave(L)
    for p in range(P):
        q = attention.q(query[:, p]).reshape(B, L, H, dh).permute(0, 2, 1, 3)    # [B, H, L, dh]
        scores = q @ keys.transpose(-2, -1) / dh ** 0.5                           # [B, H, L, P L]
        allowed = (person_of_key != p).view(1, 1, 1, -1) & valid.reshape(B, 1, 1, P * L)
        weights = torch.softmax(scores.masked_fill(~allowed, float("-inf")), -1)
        weights = torch.nan_to_num(weights)                                       # nothing allowed: zeros
        mixed = (weights @ values).permute(0, 2, 1, 3).reshape(B, L, d)
        out[:, p] = attention.out(mixed)
    return out


class CrossAttention(unittest.TestCase):
    def check(self, P, valid):
        torch.manual_seed(P)
        B, L, d, H = valid.shape[0], valid.shape[2], 16, 4
        attention = twin.Attention(d, H)
        query, source = torch.randn(B, P, L, d), torch.randn(B, P, L, d)
        kv = attention.keys_values(source.reshape(B * P, L, d))
        others = tuple(twin.others_of(t, P, 3) for t in kv)
        allowed = twin.others_of(valid.reshape(B * P, 1, L), P, 2)
        with torch.no_grad():
            got = attention.attend(query.reshape(B * P, L, d), others, allowed).view(B, P, L, d)
            want = masked_cross_attention(attention, query, source, valid)
        self.assertLess((got - want).abs().max().item(), 1e-5)
        # It is not the identity of something trivial: the other people's keys matter.
        moved = source.clone()
        moved[:, 0] += 1.0
        kv = attention.keys_values(moved.reshape(B * P, L, d))
        with torch.no_grad():
            changed = attention.attend(query.reshape(B * P, L, d), tuple(twin.others_of(t, P, 3) for t in kv), allowed).view(B, P, L, d)
        self.assertGreater((changed[:, 1] - got[:, 1]).abs().max().item(), 1e-3)
        self.assertLess((changed[:, 0] - got[:, 0]).abs().max().item(), 1e-6)  # person 0 never reads itself

    def test_two_people_all_valid(self):
        self.check(2, torch.ones(2, 2, 5, dtype=torch.bool))

    def test_two_people_with_padding_and_a_person_with_nothing_to_read(self):
        valid = torch.ones(2, 2, 5, dtype=torch.bool)
        valid[0, 1, 3:] = False
        valid[1, 0] = False  # person 1 of sample 1 reads nothing: zeros, as in the plain form
        self.check(2, valid)

    def test_three_people_each_read_both_others(self):
        valid = torch.ones(2, 3, 4, dtype=torch.bool)
        valid[1, 2, :2] = False
        self.check(3, valid)

    def test_others_of_orders_the_other_people(self):
        t = torch.arange(6).view(6, 1).float()  # B = 2 samples of P = 3 people, row = person id
        self.assertEqual(twin.others_of(t, 3, 1).tolist(), [[1, 2], [0, 2], [0, 1], [4, 5], [3, 5], [3, 4]])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
