			<qn_method type="$qn_method">
				<max_ups>$max_ups</max_ups>
			</qn_method>
