"""Contact-map values, noise floor, binarisation and the batched map vs a loop."""

from __future__ import annotations

import torch

from c2g_core.geometry import binarize_contact, compute_contact_map, contact_from_distance, remove_noise


def test_contact_values_match_the_paper() -> None:
    d = torch.tensor([0.0, 0.0025, 0.005, 0.01, 0.02, 0.03], dtype=torch.float64)
    c = contact_from_distance(d)
    expected = torch.tensor([1.0, 0.755, 0.538, 0.238, 0.036, 0.005], dtype=torch.float64)
    torch.testing.assert_close(c, expected, atol=1e-3, rtol=0)
    # Same as the sigmoid form in the official code: 1 - 2 (sigmoid(2 d_cm) - 0.5).
    torch.testing.assert_close(c, 1 - 2 * (torch.sigmoid(2 * 100 * d) - 0.5))


def test_remove_noise_and_binarize() -> None:
    c = torch.tensor([0.0, 0.04, 0.05, 0.0501, 0.39, 0.4, 0.9])
    assert torch.equal(remove_noise(c), torch.tensor([0.0, 0.0, 0.0, 0.0501, 0.39, 0.4, 0.9]))
    assert binarize_contact(c).tolist() == [False, False, False, False, False, True, True]
    # Thresholds in distance terms: 0.05 floor at 1.83 cm, 0.4 threshold at 0.693 cm.
    kept = remove_noise(contact_from_distance(torch.tensor([0.0182, 0.0184])))
    assert kept[0] > 0.05 and kept[1] == 0.0
    assert contact_from_distance(torch.tensor(0.00692)) >= 0.4 > contact_from_distance(torch.tensor(0.00694))


def test_compute_contact_map_matches_loop_and_subset() -> None:
    gen = torch.Generator().manual_seed(3)
    pts = (0.05 * torch.randn(2, 15, 3, generator=gen, dtype=torch.float64)).requires_grad_()
    hand = (0.05 * torch.randn(2, 40, 3, generator=gen, dtype=torch.float64)).requires_grad_()
    ids = torch.tensor([0, 5, 7, 39])
    for sel in (None, ids):
        c = compute_contact_map(pts, hand, vert_ids=sel)
        g_fast = torch.autograd.grad(c.sum(), (pts, hand))
        ref_hand = hand if sel is None else hand[:, sel]
        loop = torch.stack(
            [
                torch.stack([1 - torch.tanh(100 * (ref_hand[b] - pts[b, i]).norm(dim=-1).min()) for i in range(15)])
                for b in range(2)
            ]
        )
        g_slow = torch.autograd.grad(loop.sum(), (pts, hand))
        torch.testing.assert_close(c, loop)
        for a, b in zip(g_fast, g_slow, strict=True):
            torch.testing.assert_close(a, b)


def test_cutoff_gives_the_denoised_map_and_its_gradient() -> None:
    from c2g_core.geometry.contact import contact_cutoff

    gen = torch.Generator().manual_seed(3)
    pts = torch.rand(2, 3000, 3, generator=gen, dtype=torch.float64) * 0.1
    verts = (torch.rand(2, 60, 3, generator=gen, dtype=torch.float64) * 0.1).requires_grad_(True)
    cut = contact_cutoff()
    assert remove_noise(contact_from_distance(torch.tensor(cut))).item() == 0.0  # float32, as in refinement
    assert remove_noise(contact_from_distance(torch.tensor(cut - 1e-5))).item() > 0.0
    exact = remove_noise(compute_contact_map(pts, verts))
    fast = remove_noise(compute_contact_map(pts, verts, cutoff_m=cut))
    torch.testing.assert_close(fast, exact)
    assert 0 < int((exact > 0).sum()) < exact.numel()
    w = torch.rand(2, 3000, generator=gen, dtype=torch.float64)
    g_exact, g_fast = (torch.autograd.grad((m * w).sum(), verts)[0] for m in (exact, fast))
    torch.testing.assert_close(g_fast, g_exact)


def test_prior_map_searched_only_where_the_whole_hand_is_near_is_the_same_map() -> None:
    """What refinement does: C'' against the prior vertices, searched only at the points whose nearest vertex of
    the whole hand is within the cut-off, equals the full search in value and gradient (bit for bit)."""
    from c2g_core.geometry import load_object
    from c2g_core.geometry.contact import contact_cutoff, hand_contact_map
    from c2g_core.geometry.nn import nearest_points
    from c2g_core.hand import default_hand

    hand = default_hand()
    gen = torch.Generator().manual_seed(7)
    with torch.no_grad():
        verts = hand(0.3 * torch.randn(2, 3, generator=gen), 0.3 * torch.randn(2, 45, generator=gen)).vertices
    verts.requires_grad_(True)
    ball = torch.as_tensor(load_object("sphere").points, dtype=torch.float32)[None]
    points = 2.0 * ball + verts.detach().mean(1, keepdim=True)  # a 12 cm ball round the hand
    near_all = nearest_points(points, verts.detach(), max_distance=0.03).dists <= contact_cutoff()
    full = hand_contact_map(points, verts, hand.prior_ids, fast_search=True)
    part = hand_contact_map(points, verts, hand.prior_ids, fast_search=True, maybe_near=near_all)
    assert torch.equal(part, full) and 0 < int((full > 0).sum()) and int(near_all.sum()) < near_all.numel()
    w = torch.rand(full.shape, generator=gen)
    g_full, g_part = (torch.autograd.grad((m * w).sum(), verts, retain_graph=True)[0] for m in (full, part))
    assert torch.equal(g_part, g_full)
