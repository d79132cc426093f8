"""
The pages a newcomer reads: they stand on their own in a clone, and their links hold.

A clone has no ../shared and no ERRATA.md: the paper is cited in full and the
corrections are docs/paper-notes.md, in the package's own words.
"""

from pathlib import Path
import re
import subprocess

ROOT = Path(__file__).resolve().parents[1]


def tracked_files():
    """Return every text file git knows, by path relative to the root."""
    names = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    texts = {}
    for name in names:
        try:
            texts[name] = (ROOT / name).read_text(encoding='utf-8')
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue                                # pictures, recordings
    return texts


def test_nothing_points_outside_the_clone():
    outside = re.compile(r'ERRATA\.md|\.\./shared|shared/paper')
    found = [f'{name}:{text[:match.start()].count(chr(10)) + 1}'
             for name, text in tracked_files().items() if name != 'test/test_docs.py'
             for match in outside.finditer(text)]
    assert found == []


def test_the_paper_is_cited_in_full_and_its_notes_are_ours():
    readme = (ROOT / 'README.md').read_text()
    notes = (ROOT / 'docs' / 'paper-notes.md').read_text()
    for page in (readme, notes):
        for part in ('Avetisyan', 'Stepanyan', 'Reachable Configurations of a Two-Link '
                     'Manipulator under Time-Optimal Control with Angular Velocity '
                     'Constraints', '10.7868/S1608303226070067'):
            assert part in ' '.join(re.sub(r'^> ?', '', page, flags=re.M).split()), part
    # every correction and note has its entry and its test; every citation in the code
    # names an entry that exists
    entries = set(re.findall(r'^\*\*([CN]\d)\. ', notes, re.M))
    assert entries == {f'C{i}' for i in range(1, 8)} | {f'N{i}' for i in range(1, 6)}
    tests = (ROOT / 'test' / 'test_errata.py').read_text()
    tested = {entry.upper() for name in re.findall(r'^def test_((?:[cn]\d_)+)', tests, re.M)
              for entry in name.strip('_').split('_')}
    assert tested == entries
    cited = {entry for name, text in tracked_files().items() if name.endswith('.py')
             for entry in re.findall(r'paper-notes(?:\.md)?,? ([CN]\d)', text)}
    assert cited and cited <= entries


PAGES = ['README.md', 'CONTRIBUTING.md', 'CHANGELOG.md', *sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / 'docs').glob('*.md'))]


def _prose(text):
    """Return the Markdown without code blocks and code spans (links there are code)."""
    text = re.sub(r'^```.*?^```', '', text, flags=re.M | re.S)
    return re.sub(r'`[^`\n]*`', '', text)


def anchors(text):
    """Return the anchors GitHub makes of a page's headings (and its explicit ids)."""
    found = set(re.findall(r'<a id="([^"]+)"', text))
    counts = {}
    for line in re.sub(r'^```.*?^```', '', text, flags=re.M | re.S).splitlines():
        match = re.match(r'#{1,6} (.*)', line)
        if not match:
            continue
        title = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', match.group(1))    # links: their text
        title = title.replace('\\', '').lower()
        slug = re.sub(r'[^\w\- ]', '', title).replace(' ', '-')
        n = counts.get(slug, 0)
        counts[slug] = n + 1
        found.add(slug if n == 0 else f'{slug}-{n}')
    return found


def test_github_anchors_are_made_as_github_makes_them():
    text = ("# Top\n## The paper's relay and R(M\\*)\n```\n# not a heading\n```\n"
            '## What `x_y` does, (twice)\n## Top\n')
    assert anchors(text) == {'top', 'the-papers-relay-and-rm', 'what-x_y-does-twice', 'top-1'}


def test_every_relative_link_and_picture_of_the_pages_resolves():
    broken = []
    for page in PAGES:
        path = ROOT / page
        text = path.read_text(encoding='utf-8')
        for target in re.findall(r'!?\[[^\]]*\]\(([^)\s]+)\)', _prose(text)):
            if re.match(r'[a-z]+:', target):              # https:, mailto:: not ours
                continue
            file, _, anchor = target.partition('#')
            linked = (path.parent / file).resolve() if file else path
            if not linked.exists():
                broken.append(f'{page}: {target} (no such file)')
            elif anchor and linked.suffix == '.md' and anchor not in anchors(linked.read_text()):
                broken.append(f'{page}: {target} (no such heading)')
    assert broken == []


def test_the_pages_are_linked_from_the_readme():
    readme = (ROOT / 'README.md').read_text()
    linked = {target.partition('#')[0] for target in re.findall(r'\]\(([^)\s]+)\)', readme)}
    assert set(PAGES) - {'README.md'} <= linked
    assert len(readme.splitlines()) <= 250           # a README, the rest in docs/
