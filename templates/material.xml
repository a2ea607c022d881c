		<material id="$id" name="$name" type="$type">
			<density>$density</density>
			<E>$E</E>
			<v>$v</v>
		</material>
