"""The README and docs/ as a reader meets them: every relative link reaches a file (and its
heading, for a link with #), every command the README shows exists (its --help runs), and
the README stays a page that leads (at most 300 lines)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
LINK = re.compile(r'\[[^\]]*\]\(([^)\s]+)\)')


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    return re.sub(r'[^\w\- ]', '', heading.strip().lower()).replace(' ', '-')


def anchors(page: Path) -> set:
    text = re.sub(r'```.*?```', '', page.read_text(), flags=re.S)
    return {anchor(m.group(1)) for m in re.finditer(r'^#+ (.*)$', text, flags=re.M)}


def links(page: Path) -> list:
    text = re.sub(r'```.*?```', '', page.read_text(), flags=re.S)
    return [target for target in LINK.findall(text)
            if not re.match(r'^[a-z]+:', target)]


@pytest.mark.parametrize('page', PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(page):
    for target in links(page):
        path, _, fragment = target.partition('#')
        destination = (page.parent / path).resolve() if path else page
        assert destination.exists(), f'{page.name}: {target}: no such file'
        if fragment:
            assert destination.suffix == '.md' and fragment in anchors(destination), \
                f'{page.name}: {target}: no such heading'


def test_the_readme_leads_in_at_most_300_lines_and_cites_nothing_outside():
    text = (ROOT / 'README.md').read_text()
    assert len(text.splitlines()) <= 300
    for page in PAGES:
        assert 'shared/' not in page.read_text(), f'{page.name} cites a file outside the repo'


def _readme_commands() -> list:
    blocks = re.findall(r'```sh\n(.*?)```', (ROOT / 'README.md').read_text(), flags=re.S)
    return [line.split('#')[0].strip() for block in blocks for line in block.splitlines()
            if line.strip() and not line.startswith(' ')]


def test_every_command_the_readme_shows_exists():
    from pneumatic_suspension.cli import main
    makefile = (ROOT / 'Makefile').read_text()
    commands = _readme_commands()
    assert commands
    for command in commands:
        words = command.split()
        if words[0] == 'make':
            assert re.search(rf'^{words[1]}:', makefile, flags=re.M), command
        elif words[0] == 'pneumatic-suspension':
            with pytest.raises(SystemExit) as stop:
                main([words[1], '--help'])
            assert stop.value.code == 0, command
        elif words[0] == 'python':
            script = ROOT / words[1]
            run = subprocess.run([sys.executable, str(script), '--help'], capture_output=True,
                                 text=True, timeout=300)
            assert run.returncode == 0 and 'usage' in run.stdout, (command, run.stderr)
        else:
            raise AssertionError(f'a README command of no known kind: {command}')
