"""Test-only helpers shared by several tiers (processes of peers, compose and namespace hosts,
the headless browser, hypothesis strategies, config samples). Imported as
``tests.support.<module>``; nothing in the product imports them."""
