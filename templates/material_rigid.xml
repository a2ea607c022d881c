		<material id="$id" name="$name" type="rigid body">
			<density>$density</density>
			<E>$E</E>
			<v>$v</v>
		</material>
